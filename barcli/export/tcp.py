"""TCP paths of a plan's Cartesian primitives: where the tool centre point goes, for people and Rhino.

A Cartesian action (a linear phase: pick, place approach/retreat, extrude and its approach/retreat)
moves the TCP along a straight line; transit and transfer are free joint-space motions whose TCP
path means little. ``Action.tcp_path`` holds the TCP position (m, world frame) at every trajectory point of
each Cartesian action, by forward kinematics of the cell, so gh_bridge and ``barcli export 3dm``
draw them without the robot model.
"""

from __future__ import annotations

from typing import Optional

import numpy as np

from ..errors import ExportError
from ..model.plan import Action, Plan
from .speeds import action_tcp_speed


def is_cartesian(action: Action, where: str = "") -> bool:
    """Is this a straight-line TCP motion? The rule of the time parameterisation
    (:func:`barcli.export.speeds.action_tcp_speed`): the actions it caps at a TCP speed (linear phases)."""
    return action_tcp_speed(action, None, where) is not None


def action_tcp_path(action: Action, kin, where: str = "") -> Optional[list[tuple[float, float, float]]]:
    """TCP positions (m, world) at the trajectory points of a Cartesian action, else None.

    ``kin``: a :class:`barcli.robot.RobotKinematics`; the trajectory may name its joints in any order.
    """
    traj = action.trajectory
    if not is_cartesian(action, where) or traj is None or not traj.points:
        return None
    names = list(traj.joint_names)
    missing = [n for n in kin.joint_names if n not in names]
    if missing:
        raise ExportError(f"trajectory lacks joint(s) {', '.join(missing)} of the cell", where=where)
    order = [names.index(n) for n in kin.joint_names]
    for k, p in enumerate(traj.points):
        if len(p.joint_values) != len(names):
            raise ExportError(f"point {k} has {len(p.joint_values)} joint values for {len(names)} joints", where=where)
    q = np.array([[p.joint_values[i] for i in order] for p in traj.points], dtype=float)
    pos = np.asarray(kin.fk(q))[:, :3, 3]
    return [(float(x), float(y), float(z)) for x, y, z in pos]


def add_tcp_paths(plan: Plan, kin) -> Plan:
    """A copy of ``plan`` whose Cartesian actions carry ``tcp_path`` (FK of their trajectories) and
    whose other actions carry none."""
    steps = []
    for si, step in enumerate(plan.steps):
        actions = [act.model_copy(update={"tcp_path": action_tcp_path(act, kin, f"$.data.steps[{si}].actions[{ai}]")})
                   for ai, act in enumerate(step.actions)]
        steps.append(step.model_copy(update={"actions": actions}))
    return plan.model_copy(update={"steps": steps})
