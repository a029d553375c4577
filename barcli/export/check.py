"""Independent plan checker: re-verifies a plan file against its design and cell, trusting nothing in it.

What is checked (each failure is a :class:`Problem` naming the step, element, action, time; its
``step`` is the 0-based ``Step.index``, the text of :meth:`Problem.line` and of the messages counts
steps from 1, as a person does):

- **sequence**: every element of the design is built exactly once, ``plan.sequence`` is the order
  of the steps, ``Step.index`` runs 0..n-1;
- **joins**: each primitive starts where the previous one ended (also across steps);
- **limits**: every configuration within the joint limits; times strictly increasing; velocities
  and accelerations recomputed by finite differences from positions and times
  (:func:`barcli.export.timing.finite_differences`) within the robot's limits, track included;
- **grasp**: a held element is the step's element, the gripper is closed while holding it, and
  at the end of the last held motion the bar (TCP pose by our FK x the plan's grasp) lies on its
  design axis (a plan made with ``compensate_deflection``: within ``COMPENSATED_POSE_TOL`` of the
  compensated pose we recompute, :func:`compensated_poses`, the extrusion likewise); a phase that traces the element (``Phase.traces``: the extrude motion) runs from
  node to node. Template and phase properties are the processes' declarations
  (:mod:`barcli.export.phases`), never tests of their names;
- **insertion length**: an action whose phase's contact is ``insert`` (the held bar may touch its
  joined bars) moves the held bar at most the rule's ``insertion_length`` (the plan's, else the
  default) + ``INSERT_LENGTH_TOL``: the larger displacement of its two axis ends (our FK x the
  plan's grasp, at every configuration and along every segment at ``angle_step``) from where they
  are at the release (the end of the step's last held action), never the plan's own figures;
- **TCP paths**: a stored ``Action.tcp_path`` is the TCP (our FK) of every point of its trajectory;
- **collisions** and **clearance**: every configuration and every segment between consecutive ones,
  re-checked at ``resolution`` (default 5 mm of TCP / held-bar travel and 0.5 deg per joint, twice
  as fine as the planner's 1 cm / 1 deg), with the held bar attached, the partial structure built
  (plus the element itself once it is placed, and the part of an extruded element printed so far),
  against the contact rule of each action's phase (``barcli.collision.contact``: the kind its
  template's ``Phase`` declares; the ``clearance``, ``insertion_length`` and ``contact_tolerance``
  the plan records, the defaults for a plan that records none). Distances are measured exactly, on
  the true shapes (``CollisionWorld(exact=True)``: fresh closest points of every pair within 10 mm),
  not by the planner's inflated shapes; the smallest clearance of every step is reported;
  every built bar where our own FEA of that partial structure puts it (:func:`deformed_poses`: a
  cylinder on its displaced chord grown to contain the bent bar, 81 stations; a plan that says it
  was made with ``deformed_collision`` off is checked at the design poses as well);
- **deformation**: every partial structure re-analysed by the FEA, max translation within the
  tolerance (``--tolerance`` or the plan's ``tolerance``);
- **fit-up**: every step's fit-up gap (:mod:`barcli.fea.fitup`) recomputed with our own structural
  model; a recorded ``fit_up_gap`` more than ``FIT_UP_TOL`` from it is a problem (a step that
  records none is reported, not flagged: plans made before barcli recorded gaps).
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field
from typing import Callable, Optional

import numpy as np

from ..errors import ExportError
from ..model import BarNetwork, Plan, RobotCell
from .phases import action_phase
from .timing import finite_differences

DEFAULT_RESOLUTION = 0.005  # m of TCP / held-bar travel between checked configurations
DEFAULT_ANGLE_STEP = math.radians(0.5)  # rad per joint between checked configurations
JOIN_TOL = 1e-6  # rad / m between the end of one primitive and the start of the next
LIMIT_TOL = 1e-9  # rad / m beyond a joint limit
RATE_TOL = 1e-4  # relative, on velocity and acceleration limits (times are stored to the nanosecond)
POSE_TOL = 1e-3  # m, placed bar / extrusion end against the design
COMPENSATED_POSE_TOL = 1e-5  # m, placed bar / extrusion end against its recomputed compensated pose
TCP_PATH_TOL = 1e-6  # m, a stored TCP path point against the FK of its configuration
FIT_UP_TOL = 1e-9  # m, recorded fit-up gap against the recomputed one
INSERT_LENGTH_TOL = 1e-6  # m, held-bar travel of an insert phase beyond the rule's insertion_length
DEFORMED_STATIONS = 81  # displaced axis stations per bar of our deformed collision bodies


@dataclass(frozen=True)
class Problem:
    """One reason a plan is not sound."""

    # sequence | join | limits | velocity | acceleration | timing | grasp | tcp path | collision | clearance
    # | deformation | fit-up | insertion
    kind: str
    message: str
    step: Optional[int] = None  # Step.index (0-based); printed 1-based
    element: Optional[int] = None
    action: Optional[int] = None
    template: str = ""
    time: Optional[float] = None  # s from the start of the action

    def line(self) -> str:
        where = []
        if self.step is not None:
            where.append(f"step {self.step + 1}" + (f" (element {self.element})" if self.element is not None else ""))
        if self.action is not None:
            where.append(f"action {self.action} {self.template}".rstrip())
        if self.time is not None:
            where.append(f"t={self.time:.3f} s")
        return (", ".join(where) + ": " if where else "") + f"{self.kind}: {self.message}"

    def as_dict(self) -> dict:
        return {"kind": self.kind, "message": self.message, "step": self.step, "element": self.element,
                "action": self.action, "template": self.template, "time": self.time}


@dataclass
class CheckReport:
    problems: list[Problem] = field(default_factory=list)
    configurations_checked: int = 0
    segments_checked: int = 0
    structures_analysed: int = 0
    max_deformation: float = 0.0
    max_deformation_step: Optional[int] = None
    fit_up_gaps: list[dict] = field(default_factory=list)   # per step: step, element, fit_up_gap_m, recorded_m
    # per step: step, element, min_clearance_m (None: nothing within the measuring range), bodies, phase
    clearances: list[dict] = field(default_factory=list)
    min_clearance: Optional[float] = None                   # m, over every step
    min_clearance_step: Optional[int] = None
    contact_rule: dict = field(default_factory=dict)        # the rule checked: clearance, insertion_length, ...
    # per insert-phase action: step, element, action, phase, travel_m (held bar to its release pose), allowed_m
    insert_travels: list[dict] = field(default_factory=list)
    max_fit_up_gap: Optional[float] = None                    # m
    max_fit_up_gap_step: Optional[int] = None
    near_robot: list[dict] = field(default_factory=list)     # per step: step, element, max_displacement_near_robot_m, recorded_m
    max_displacement_near_robot: Optional[float] = None     # m
    max_displacement_near_robot_step: Optional[int] = None
    seconds: float = 0.0
    skipped: list[str] = field(default_factory=list)

    @property
    def ok(self) -> bool:
        return not self.problems

    def kinds(self) -> set[str]:
        return {p.kind for p in self.problems}

    def as_dict(self) -> dict:
        return {"sound": self.ok, "problems": [p.as_dict() for p in self.problems],
                "configurations_checked": self.configurations_checked, "segments_checked": self.segments_checked,
                "structures_analysed": self.structures_analysed, "max_deformation": self.max_deformation,
                "max_deformation_step": self.max_deformation_step, "max_fit_up_gap": self.max_fit_up_gap,
                "max_fit_up_gap_step": self.max_fit_up_gap_step, "fit_up_gaps": self.fit_up_gaps,
                "max_displacement_near_robot": self.max_displacement_near_robot,
                "max_displacement_near_robot_step": self.max_displacement_near_robot_step,
                "near_robot": self.near_robot,
                "min_clearance": self.min_clearance, "min_clearance_step": self.min_clearance_step,
                "clearances": self.clearances, "contact_rule": self.contact_rule,
                "insert_travels": self.insert_travels,
                "seconds": self.seconds, "skipped": self.skipped}


# ------------------------------------------------------------------------------------------ pieces

def check_sequence(plan: Plan, network: BarNetwork) -> list[Problem]:
    """Every element exactly once, the sequence in step order, steps numbered 0..n-1."""
    out = []
    ids = set(network.bar_ids)
    seen: dict[int, int] = {}
    for k, step in enumerate(plan.steps):
        if step.index != k:
            out.append(Problem("sequence", f"its index is {step.index}, expected {k} (steps[{k}].index, 0-based)",
                               step=k, element=step.element))
        if step.element not in ids:
            out.append(Problem("sequence", "element is not in the design", step=k, element=step.element))
        elif step.element in seen:
            out.append(Problem("sequence", f"element built twice (also at step {seen[step.element] + 1})",
                               step=k, element=step.element))
        seen.setdefault(step.element, k)
    missing = sorted(ids - set(seen))
    if missing:
        out.append(Problem("sequence", f"{len(missing)} element(s) never built: "
                           + ", ".join(map(str, missing[:20])) + (" ..." if len(missing) > 20 else "")))
    if plan.sequence and list(plan.sequence) != [s.element for s in plan.steps]:
        out.append(Problem("sequence", "plan.sequence differs from the order of the steps"))
    return out


def _configs(traj, kin_names: tuple[str, ...]) -> np.ndarray:
    names = list(traj.joint_names)
    if sorted(names) != sorted(kin_names):
        raise ExportError(f"trajectory joints {names} are not the cell's {list(kin_names)}")
    order = [names.index(n) for n in kin_names]
    for k, p in enumerate(traj.points):
        if len(p.joint_values) != len(names):
            raise ExportError(f"point {k} has {len(p.joint_values)} joint values for {len(names)} joints")
    return np.array([[p.joint_values[i] for i in order] for p in traj.points], dtype=float)


def _placed_before(step, ai: int, phases: list) -> bool:
    """Is the step's element in place during action ``ai`` (not held by it): held by an earlier action
    (and so released), or an earlier action's phase builds it (``Phase.builds``: printed, laid)?
    ``phases``: the declared phase of each action of the step."""
    if step.actions[ai].attached == step.element:
        return False
    return any(prev.attached == step.element or phases[k].builds for k, prev in enumerate(step.actions[:ai]))


def _step_phases(step) -> list:
    """The declared phase of each action of a step (ExportError for a template no process declares)."""
    return [action_phase(a, f"$.data.steps[{step.index}].actions[{k}]") for k, a in enumerate(step.actions)]


def check_motion_limits(plan: Plan, kin, problems: list[Problem]) -> dict[tuple[int, int], tuple[np.ndarray, np.ndarray]]:
    """Joins, joint limits, timing, velocities and accelerations; returns the configs and times per action."""
    out: dict[tuple[int, int], tuple[np.ndarray, np.ndarray]] = {}
    vmax = np.asarray(kin.max_velocity, dtype=float)
    amax = np.asarray(kin.max_acceleration, dtype=float)
    lo, hi = np.asarray(kin.lower), np.asarray(kin.upper)
    names = tuple(kin.joint_names)
    prev_end = None
    prev_where = None
    for step in plan.steps:
        for ai, act in enumerate(step.actions):
            tr = act.trajectory
            if tr is None or not tr.points:
                continue
            ctx = dict(step=step.index, element=step.element, action=ai, template=act.template)
            try:
                q = _configs(tr, names)
            except ExportError as e:
                problems.append(Problem("limits", e.message, **ctx))
                continue
            t = np.array([p.time_from_start.seconds for p in tr.points])
            out[(step.index, ai)] = (q, t)
            if prev_end is not None:
                gap = float(np.max(np.abs(q[0] - prev_end)))
                if gap > JOIN_TOL:
                    j = int(np.argmax(np.abs(q[0] - prev_end)))
                    problems.append(Problem("join", f"starts {gap:.3g} ({names[j]}) away from where {prev_where} "
                                            "ended", time=0.0, **ctx))
            prev_end, prev_where = q[-1], f"step {step.index + 1} action {ai}"
            below = q < lo - LIMIT_TOL
            above = q > hi + LIMIT_TOL
            if below.any() or above.any():
                k, j = map(int, np.argwhere(below | above)[0])
                bound = lo[j] if below[k, j] else hi[j]
                problems.append(Problem("limits", f"joint {names[j]} = {q[k, j]:.6g} beyond its limit {bound:.6g}",
                                        time=float(t[k]), **ctx))
            if len(q) < 2:
                continue
            dt = np.diff(t)
            if np.any(dt <= 0):
                k = int(np.argmax(dt <= 0))
                problems.append(Problem("timing", f"time_from_start does not increase at point {k + 1} "
                                        "(is the plan timed?)", time=float(t[k + 1]), **ctx))
                continue
            v, a = finite_differences(q, t)
            rv = np.abs(v) / vmax
            ra = np.abs(a) / amax
            if rv.max() > 1 + RATE_TOL:
                k, j = map(int, np.unravel_index(np.argmax(rv), rv.shape))
                problems.append(Problem("velocity", f"joint {names[j]} moves at {abs(v[k, j]):.4g} > its limit "
                                        f"{vmax[j]:.4g} between points {k} and {k + 1}", time=float(t[k]), **ctx))
            if ra.max() > 1 + RATE_TOL:
                k, j = map(int, np.unravel_index(np.argmax(ra), ra.shape))
                problems.append(Problem("acceleration", f"joint {names[j]} accelerates at {abs(a[k, j]):.4g} > its "
                                        f"limit {amax[j]:.4g} at point {k}", time=float(t[k]), **ctx))
    return out


def compensated_poses(plan: Plan, network: BarNetwork) -> dict[int, np.ndarray]:
    """Element -> 4x4 rigid motion of its design pose to where a compensating planner must place it,
    recomputed with our own StructuralModel (:func:`barcli.fea.compensation` onto the partial
    structure before it; extrusion: from the start node its extrude action prints from)."""
    from ..fea import StructuralModel, compensation
    from .fitup import from_node, start_nodes

    net = network.in_metres()
    model = StructuralModel.from_network(net)
    starts = start_nodes(plan)
    ids = set(net.bar_ids)
    out: dict[int, np.ndarray] = {}
    built: list[int] = []
    for step in plan.steps:
        if step.element not in ids or step.element in out:
            continue
        c = compensation(model, net, built, step.element, from_node=from_node(plan.process), start_node=starts.get(step.element))
        out[step.element] = np.eye(4) if c is None else c.transform
        built.append(step.element)
    return out


def check_grasps(plan: Plan, network: BarNetwork, kin, configs, problems: list[Problem],
                 placements: Optional[dict[int, np.ndarray]] = None) -> None:
    """Held element = step element, gripper closed while holding, placed bar on its design axis, or
    with ``placements`` (element -> 4x4, :func:`compensated_poses`) at its compensated pose to
    ``COMPENSATED_POSE_TOL``."""
    ids = set(network.bar_ids)
    for step in plan.steps:
        last_held = None
        phases = _step_phases(step)
        for ai, act in enumerate(step.actions):
            ctx = dict(step=step.index, element=step.element, action=ai, template=act.template)
            if act.attached is not None:
                if act.attached != step.element:
                    problems.append(Problem("grasp", f"holds element {act.attached}, not the step's element", **ctx))
                    continue
                if act.grasp is None:
                    problems.append(Problem("grasp", "holds the element but gives no grasp frame", **ctx))
                    continue
                if act.tool_on is False:
                    problems.append(Problem("grasp", "holds the element with the gripper open", **ctx))
                if last_held is not None and not np.allclose(last_held[1].grasp.matrix(), act.grasp.matrix(),
                                                             atol=1e-9):
                    problems.append(Problem("grasp", f"the grasp changes while the bar is held (action "
                                            f"{last_held[0]} to {ai}): the bar would slip in the gripper", **ctx))
                last_held = (ai, act)
            if phases[ai].traces and act.direction is not None and (step.index, ai) in configs \
                    and step.element in ids:
                q, t = configs[(step.index, ai)]
                _check_extrude(network, step, ai, act, kin, q, t, problems,
                               None if placements is None else placements.get(step.element))
        if last_held is not None and step.element in ids and (step.index, last_held[0]) in configs:
            ai, act = last_held
            q, t = configs[(step.index, ai)]
            bar = network.bar(step.element)
            p0, p1 = np.asarray(bar.axis.start), np.asarray(bar.axis.end)
            C = None if placements is None else placements.get(step.element)
            if C is not None:
                p0, p1 = C[:3, :3] @ p0 + C[:3, 3], C[:3, :3] @ p1 + C[:3, 3]
            ends = _bar_ends(kin.fk(q[-1]) @ act.grasp.matrix(), 0.5 * bar.axis.length)[0]
            err = min(max(np.linalg.norm(ends[0] - p0), np.linalg.norm(ends[1] - p1)),
                      max(np.linalg.norm(ends[0] - p1), np.linalg.norm(ends[1] - p0)))
            tol, what, nd = (POSE_TOL, "design axis", 1) if C is None else (COMPENSATED_POSE_TOL, "compensated pose", 3)
            if err > tol:
                problems.append(Problem("grasp", f"at release the bar is {err * 1000:.{nd}f} mm from its {what} "
                                        f"(tolerance {tol * 1000:.3g} mm)", step=step.index, element=step.element,
                                        action=ai, template=act.template, time=float(t[-1])))


def check_tcp_paths(plan: Plan, kin, configs, problems: list[Problem]) -> None:
    """A stored ``Action.tcp_path`` (what Rhino and Grasshopper draw) is the TCP of every point of its
    trajectory, by our own FK, to ``TCP_PATH_TOL``."""
    for step in plan.steps:
        for ai, act in enumerate(step.actions):
            if act.tcp_path is None or (step.index, ai) not in configs:
                continue
            q, t = configs[(step.index, ai)]
            ctx = dict(step=step.index, element=step.element, action=ai, template=act.template)
            if len(act.tcp_path) != len(q):
                problems.append(Problem("tcp path", f"{len(act.tcp_path)} TCP points for {len(q)} trajectory points",
                                        **ctx))
                continue
            err = np.linalg.norm(np.asarray(act.tcp_path, dtype=float) - kin.fk(q)[:, :3, 3], axis=1)
            k = int(np.argmax(err))
            if err[k] > TCP_PATH_TOL:
                problems.append(Problem("tcp path", f"point {k} is {err[k] * 1000:.3g} mm from the TCP of its "
                                        "configuration", time=float(t[k]), **ctx))


def _bar_ends(T: np.ndarray, half: float) -> np.ndarray:
    """(m, 2, 3) axis end points of bars whose frames (m, 4, 4) have their axis along x, centred."""
    T = np.asarray(T, dtype=float).reshape(-1, 4, 4)
    c, x = T[:, :3, 3], T[:, :3, 0]
    return np.stack([c - half * x, c + half * x], axis=1)


def _samples(q: np.ndarray, t: np.ndarray, angle_step: float) -> tuple[np.ndarray, np.ndarray]:
    """The configurations and times of a trajectory with every segment subdivided so that no joint
    moves more than ``angle_step`` (rad or m) between samples."""
    qs, ts = [q[:1]], [t[:1]]
    for k in range(len(q) - 1):
        n = max(1, int(math.ceil(float(np.max(np.abs(q[k + 1] - q[k]))) / angle_step - 1e-9)))
        s = (np.arange(1, n + 1) / n)[:, None]
        qs.append(q[k] + s * (q[k + 1] - q[k]))
        ts.append(t[k] + s[:, 0] * (t[k + 1] - t[k]))
    return np.vstack(qs), np.concatenate(ts)


def check_insert_lengths(plan: Plan, network: BarNetwork, kin, configs, problems: list[Problem],
                         angle_step: float = DEFAULT_ANGLE_STEP) -> list[dict]:
    """Every action whose declared phase's contact is ``insert`` keeps the held bar within the rule's
    ``insertion_length`` (+ ``INSERT_LENGTH_TOL``) of its release pose (see the module doc), by our own
    FK of the plan's configurations and grasp. Returns per insert action: step, element, action,
    phase, travel_m, allowed_m."""
    from ..collision import ContactRule

    allowed = ContactRule.of(plan).insertion_length
    ids = set(network.bar_ids)
    out: list[dict] = []
    for step in plan.steps:
        if step.element not in ids:
            continue
        phases = _step_phases(step)
        inserts = [ai for ai, ph in enumerate(phases) if ph.contact == "insert" and (step.index, ai) in configs]
        if not inserts:
            continue
        held = [ai for ai, a in enumerate(step.actions) if a.attached == step.element and a.grasp is not None
                and (step.index, ai) in configs]
        half = 0.5 * network.bar(step.element).axis.length
        for ai in inserts:
            act = step.actions[ai]
            ctx = dict(step=step.index, element=step.element, action=ai, template=act.template)
            phase = phases[ai].name
            if ai not in held:
                problems.append(Problem("insertion", f"phase {phase} (insert) holds no bar of the step "
                                        f"(element {step.element}): nothing to insert", **ctx))
                continue
            release = held[-1]
            q_rel = configs[(step.index, release)][0][-1]
            G = act.grasp.matrix()
            ref = _bar_ends(kin.fk(q_rel) @ step.actions[release].grasp.matrix(), half)[0]
            q, t = configs[(step.index, ai)]
            qs, ts = _samples(q, t, angle_step)
            ends = _bar_ends(kin.fk(qs) @ G, half)
            travel = np.linalg.norm(ends - ref[None], axis=-1).max(axis=1)
            k = int(np.argmax(travel))
            out.append({"step": step.index, "element": step.element, "action": ai, "phase": phase,
                        "travel_m": float(travel[k]), "allowed_m": allowed})
            if travel[k] > allowed + INSERT_LENGTH_TOL:
                problems.append(Problem(
                    "insertion", f"phase {phase} (insert): held element {step.element} travels "
                    f"{travel[k] * 1000:.3f} mm to its release pose (axis end points), more than insertion_length "
                    f"{allowed * 1000:.3f} mm (+{INSERT_LENGTH_TOL * 1000:.0e} mm); only the last insertion_length "
                    "of the place approach may touch the joined bars", time=float(ts[k]), **ctx))
    return out


def _check_extrude(network, step, ai, act, kin, q, t, problems, C: Optional[np.ndarray] = None) -> None:
    nodes = {n.id: np.asarray(n.point) for n in network.nodes}
    a, b = act.direction
    bar = network.bar(step.element)
    pa = nodes.get(a, np.asarray(bar.axis.start))
    pb = nodes.get(b, np.asarray(bar.axis.end))
    if C is not None:   # compensated: printed from the displaced start node
        pa, pb = C[:3, :3] @ pa + C[:3, 3], C[:3, :3] @ pb + C[:3, 3]
    P = kin.fk(q)[:, :3, 3]
    err = max(np.linalg.norm(P[0] - pa), np.linalg.norm(P[-1] - pb))
    tol, what, nd = (POSE_TOL, "", 1) if C is None else (COMPENSATED_POSE_TOL, " (compensated)", 3)
    if err > tol:
        problems.append(Problem("grasp", f"extrusion runs {err * 1000:.{nd}f} mm off its nodes{what} {a} -> {b}",
                                step=step.index, element=step.element, action=ai, template=act.template))


def deformed_poses(model, network: BarNetwork, built, stations: int = DEFORMED_STATIONS) -> Optional[dict]:
    """Where our FEA puts the bars of the partial structure ``built`` (element -> ``BarPose``), computed
    here, not by the planner's code: per bar the cylinder on the displaced chord, grown by the largest
    distance of ``stations`` displaced axis stations and the mesh nodes from the chord, plus the
    stretch and r sin(largest tilt of a station segment); joint slack = contact point displacement +
    growth. None: empty or infeasible partial structure (design poses)."""
    from ..collision import BarPose
    from ..errors import StructureError

    ids = sorted(int(b) for b in built)
    if not ids:
        return None
    try:
        shape = model.deformed(ids)
    except StructureError:
        return None
    net = network.in_metres()
    out = {}
    for b in ids:
        bar = net.bar(b)
        p0, p1 = np.asarray(bar.axis.start, float), np.asarray(bar.axis.end, float)
        t = np.linspace(0.0, 1.0, stations)[:, None]
        axis = shape.displaced(b, p0 + t * (p1 - p0))
        pts = np.vstack([axis, shape.displaced(b, shape.bars[b].node_points)])
        a, e = axis[0], axis[-1]
        d = e - a
        L = float(np.linalg.norm(d))
        u = d / L
        along = (pts - a) @ u
        radial = float(np.linalg.norm(pts - a - np.outer(along, u), axis=1).max())
        beyond = float(max(0.0, -along.min(), along.max() - L))        # axis points past the chord's ends
        seg = np.diff(axis, axis=0)
        sin_tilt = float(np.linalg.norm(np.cross(seg / np.linalg.norm(seg, axis=1)[:, None], u), axis=1).max())
        grow = radial + beyond + max(0.0, 0.5 * (L - bar.axis.length)) + bar.radius * sin_tilt
        slack = {}
        for j, jt in enumerate(net.joints):
            for side in (0, 1):
                if jt.bars[side] == b:
                    moved = float(np.linalg.norm(shape.displacement(b, np.asarray(jt.points[side], float))))
                    slack[j] = max(slack.get(j, 0.0), moved) + grow
        out[b] = BarPose(start=a, end=e, grow=grow, joint_slack=slack)
    return out


def _phase_contacts(act, ph, element: int, network: BarNetwork):
    """(phase name, its Contact, the Contact of its first configuration and segment) of an action whose
    declared phase is ``ph`` (``barcli.motion.templates.Phase``: ``contact``, ``first_contact``)."""
    from ..collision import Contact

    printing = None
    if ph.contact == "nozzle" and ph.builds and act.direction is not None:  # the part printed so far stands
        nodes = {n.id: n.point for n in network.nodes}
        bar = network.bar(element)
        a = act.direction[0]
        start = nodes.get(a, bar.axis.start if a == 0 else bar.axis.end)
        printing = tuple(float(v) for v in start)
    contact = Contact(ph.contact, None if ph.contact == "clear" else element, printing)
    first = contact if ph.first_contact is None else Contact(ph.first_contact, element)
    return ph.name, contact, first


def check_collisions(plan: Plan, network: BarNetwork, cell: RobotCell, kin, configs, report: CheckReport,
                     resolution: float = DEFAULT_RESOLUTION, angle_step: float = DEFAULT_ANGLE_STEP,
                     progress: Optional[Callable[[int, int], None]] = None, deformed: bool = True) -> None:
    """Re-check every configuration and segment at ``resolution`` against the contact rule (see module
    doc); ``deformed``: built bars where our FEA of each partial structure puts them."""
    from ..collision import ContactRule, CollisionWorld
    from ..fea import StructuralModel

    rule = ContactRule.of(plan)
    report.contact_rule = {**rule.as_dict(), "recorded": plan.clearance is not None}
    ids = set(network.bar_ids)
    built: list[int] = []
    model = StructuralModel.from_network(network) if deformed else None
    poses: dict[frozenset, Optional[dict]] = {}
    design_too = plan.deformed_collision is False
    with CollisionWorld(cell, network, kinematics=kin, rule=rule, exact=True) as world:
        for si, step in enumerate(plan.steps):
            phases = _step_phases(step)
            low = _StepClearance()
            for ai, act in enumerate(step.actions):
                if (step.index, ai) not in configs:
                    continue
                q, t = configs[(step.index, ai)]
                ctx = dict(step=step.index, element=step.element, action=ai, template=act.template)
                obstacles = set(built) & ids
                placed = _placed_before(step, ai, phases)
                if placed and step.element in ids:
                    obstacles.add(step.element)
                if model is not None:
                    key = frozenset(obstacles)
                    if key not in poses:
                        poses[key] = deformed_poses(model, network, key)
                    world.set_built(obstacles, poses[key], design_too=design_too)
                else:
                    world.set_built(obstacles)
                held = act.attached is not None and act.attached == step.element and act.grasp is not None \
                    and act.attached in ids
                if held:
                    world.attach(act.attached, act.grasp.matrix())
                else:
                    world.detach()
                if step.element not in ids:
                    continue
                phase, contact, first = _phase_contacts(act, phases[ai], step.element, network)
                hit = _first_violation(world, q, t, contact, first, resolution, angle_step, report, low, phase)
                if hit is not None:
                    when, pair, kind_of = hit
                    report.problems.append(Problem("collision" if pair.kind == "self" or pair.distance < 0 else
                                                   "clearance", _violation_text(phase, kind_of, pair, rule),
                                                   time=when, **ctx))
            if step.element in ids:
                built.append(step.element)
                report.clearances.append({"step": step.index, "element": step.element,
                                          "min_clearance_m": low.distance, "bodies": low.bodies, "phase": low.phase})
                if low.distance is not None and (report.min_clearance is None or low.distance < report.min_clearance):
                    report.min_clearance, report.min_clearance_step = low.distance, step.index
            if progress:
                progress(si + 1, len(plan.steps))
        world.detach()
        world.set_contact()

        def pose_of(key: frozenset) -> Optional[dict]:
            if key not in poses:
                poses[key] = deformed_poses(model, network, key)
            return poses[key]

        _near_robot(plan, network, world, kin, model or StructuralModel.from_network(network), resolution,
                    angle_step, pose_of if model is not None else None, report)


def _near_robot(plan: Plan, network: BarNetwork, world, kin, model, resolution: float, angle_step: float,
                poses, report: "CheckReport") -> None:
    """Per step: the largest displacement of a built bar within 0.2 m of the robot (:mod:`.nearby`),
    at our own spacing, with our own FEA and bodies; reported next to what the plan records."""
    from .nearby import displacements_near_robot

    vals = displacements_near_robot(plan, network, world, kin, model, resolution, angle_step, poses)
    for step, v in zip(plan.steps, vals):
        report.near_robot.append({"step": step.index, "element": step.element,
                                  "max_displacement_near_robot_m": v, "recorded_m": step.max_displacement_near_robot})
        if v is not None and (report.max_displacement_near_robot is None or v > report.max_displacement_near_robot):
            report.max_displacement_near_robot, report.max_displacement_near_robot_step = v, step.index


@dataclass
class _StepClearance:
    """The smallest clearance (m) measured in one step, between which bodies, in which phase."""

    distance: Optional[float] = None
    bodies: Optional[list[str]] = None
    phase: Optional[str] = None

    def add(self, pairs, phase: str) -> None:
        for p in pairs:
            if p.kind != "self" and (self.distance is None or p.distance < self.distance):
                self.distance, self.bodies, self.phase = p.distance, [p.a, p.b], phase


def _violation_text(phase: str, kind: str, pair, rule) -> str:
    """One line naming the phase and its contact kind, the bodies and how deep or how close."""
    if pair.distance < 0:
        how = f"{-pair.distance * 1000:.4f} mm deep"
    else:
        how = f"{pair.distance * 1000:.4f} mm apart"
    need = "no overlap" if pair.kind == "self" else "no contact" if pair.kind == "touch" else \
        f"clearance {pair.required * 1000:.3f} mm"
    return f"phase {phase} ({kind}): {pair.a} - {pair.b} {how} ({need})"


def _first_violation(world, q: np.ndarray, t: np.ndarray, contact, first, resolution: float, angle_step: float,
                     report: CheckReport, low: _StepClearance, phase: str):
    """(time, worst pair, contact kind) of the earliest sample along the trajectory that breaks the
    rule, or None; every sample's clearances go into ``low``."""
    n = len(q)

    def at(qs, ct):
        world.set_contact(ct)
        pairs = world.distances(qs)
        low.add(pairs, phase)
        bad = [p for p in pairs if p.violates]
        return bad[0] if bad else None

    for k in range(n):
        ct = first if k == 0 else contact
        report.configurations_checked += 1
        bad = at(q[k], ct)
        if bad is not None:
            return float(t[k]), bad, ct.kind
        if k == n - 1:
            break
        steps = world.segment_steps(q[k], q[k + 1], resolution, angle_step)
        report.segments_checked += 1
        for j in range(1, steps):
            s = j / steps
            report.configurations_checked += 1
            bad = at(q[k] + (q[k + 1] - q[k]) * s, ct)
            if bad is not None:
                return float(t[k] + s * (t[k + 1] - t[k])), bad, ct.kind
    return None


def check_deformation(plan: Plan, network: BarNetwork, tolerance: float, report: CheckReport) -> None:
    """FEA of every partial structure (after each step): feasible and max translation <= tolerance."""
    from ..fea import StructuralModel

    model = StructuralModel.from_network(network)
    ids = set(network.bar_ids)
    built: list[int] = []
    for step in plan.steps:
        if step.element not in ids or step.element in built:
            continue
        built.append(step.element)
        res = model.analyze(list(built))
        report.structures_analysed += 1
        ctx = dict(step=step.index, element=step.element)
        if not res.feasible:
            report.problems.append(Problem("deformation", f"partial structure is not stable: {res.reason}", **ctx))
            continue
        d = float(res.max_displacement)
        if d > report.max_deformation:
            report.max_deformation, report.max_deformation_step = d, step.index
        if d > tolerance * (1 + 1e-9):
            report.problems.append(Problem("deformation", f"partial structure deflects {d * 1000:.3f} mm at node "
                                           f"{res.node} (bar {res.element}) > tolerance {tolerance * 1000:.3f} mm",
                                           **ctx))


def check_fit_up(plan: Plan, network: BarNetwork, report: CheckReport) -> None:
    """Recompute every step's fit-up gap with our own StructuralModel and compare with the recorded one."""
    from ..fea import StructuralModel, fit_up
    from .fitup import from_node, start_nodes

    net = network.in_metres()
    model = StructuralModel.from_network(net)
    starts = start_nodes(plan)
    ids = set(net.bar_ids)
    built: list[int] = []
    for step in plan.steps:
        if step.element not in ids or step.element in built:
            continue
        f = fit_up(model, net, built, step.element, from_node=from_node(plan.process), start_node=starts.get(step.element))
        built.append(step.element)
        gap = None if f is None else f.gap
        report.fit_up_gaps.append({"step": step.index, "element": step.element, "fit_up_gap_m": gap,
                                   "recorded_m": step.fit_up_gap})
        if gap is not None and (report.max_fit_up_gap is None or gap > report.max_fit_up_gap):
            report.max_fit_up_gap, report.max_fit_up_gap_step = gap, step.index
        rec = step.fit_up_gap
        if rec is None:
            continue
        ctx = dict(step=step.index, element=step.element)
        if gap is None:
            report.problems.append(Problem("fit-up", f"records a fit-up gap of {rec * 1000:.6f} mm, but the partial "
                                           "structure before it is not stable", **ctx))
        elif abs(rec - gap) > FIT_UP_TOL:
            where = (f"node {f.node}" if f.node is not None else
                     f"bar {f.neighbour} (joint {f.joint})" if f.neighbour is not None else "nothing built")
            report.problems.append(Problem("fit-up", f"records a fit-up gap of {rec * 1000:.6f} mm, recomputed "
                                           f"{gap * 1000:.6f} mm (at {where})", **ctx))


# ------------------------------------------------------------------------------------------- entry

def finer_than_planner(plan: Plan, resolution: Optional[float], angle_step: Optional[float]) -> tuple[float, float]:
    """Collision-check steps: the given ones, else the defaults, at most half of what the plan says the
    planner used (``plan.meta["collision_resolution"]`` m, ``plan.meta["collision_angle_step"]`` rad)."""
    res = resolution if resolution is not None else DEFAULT_RESOLUTION
    ang = angle_step if angle_step is not None else DEFAULT_ANGLE_STEP
    meta = plan.meta or {}
    try:
        if resolution is None and meta.get("collision_resolution"):
            res = min(res, 0.5 * float(meta["collision_resolution"]))
        if angle_step is None and meta.get("collision_angle_step"):
            ang = min(ang, 0.5 * float(meta["collision_angle_step"]))
    except (TypeError, ValueError):
        raise ExportError("plan meta collision_resolution / collision_angle_step must be numbers") from None
    if not (res > 0 and ang > 0):
        raise ExportError("collision-check resolution and angle step must be positive")
    return res, ang


def check_plan(plan: Plan, network: BarNetwork, cell: RobotCell, tolerance: Optional[float] = None,
               resolution: Optional[float] = None, angle_step: Optional[float] = None,
               collisions: bool = True, deformation: bool = True,
               progress: Optional[Callable[[int, int], None]] = None) -> CheckReport:
    """Verify a plan against its design and cell; the report's ``ok`` is True when the plan is sound.

    ``tolerance`` (m) overrides ``plan.tolerance``; one of them is required for the deformation check.
    ``resolution`` (m) / ``angle_step`` (rad): collision-check steps (see :func:`finer_than_planner`).
    """
    from ..robot import RobotKinematics

    t0 = time.perf_counter()
    report = CheckReport()
    if plan.status != "solved":
        report.problems.append(Problem("sequence", f"plan status is {plan.status!r}, not 'solved'"))
    report.problems.extend(check_sequence(plan, network))
    kin = RobotKinematics.from_cell(cell)
    has_motion = any(a.trajectory is not None and a.trajectory.points for s in plan.steps for a in s.actions)
    if has_motion:
        configs = check_motion_limits(plan, kin, report.problems)
        placements = compensated_poses(plan, network) if plan.compensate_deflection else None
        check_grasps(plan, network, kin, configs, report.problems, placements)
        check_tcp_paths(plan, kin, configs, report.problems)
        report.insert_travels = check_insert_lengths(plan, network, kin, configs, report.problems,
                                                     angle_step if angle_step else DEFAULT_ANGLE_STEP)
        if collisions:
            res, ang = finer_than_planner(plan, resolution, angle_step)
            check_collisions(plan, network, cell, kin, configs, report, res, ang, progress)
        else:
            report.skipped.append("collisions (asked)")
    else:
        report.skipped.append("motion: the plan has no trajectories")
    if deformation:
        tol = tolerance if tolerance is not None else plan.tolerance
        if tol is None:
            raise ExportError("no deformation tolerance: the plan has none; give --tolerance")
        check_deformation(plan, network, float(tol), report)
        check_fit_up(plan, network, report)
    else:
        report.skipped.append("deformation (asked)")
    report.seconds = time.perf_counter() - t0
    return report
