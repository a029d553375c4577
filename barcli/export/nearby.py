"""How far the structure the robot works next to has sagged: per step, the largest displacement (m) of a
built bar that comes within ``NEAR_DISTANCE`` of the robot's swept path.

What is measured, per step: every configuration of every trajectory of the step and samples between
them (no joint moves more than ``angle_step``, the TCP and a held bar's ends no more than
``resolution`` between samples); at each, the robot links, the tool and the held bar against the
built bars of that action's partial structure (the built set without the step's element before it
is released, with it afterwards), each bar where the world stands it (deformed or design pose). A
bar counts when the signed distance between it and any of those bodies is at most ``NEAR_DISTANCE``;
its displacement is the largest nodal translation of the bar in the FEA of that partial structure.
"""

from __future__ import annotations

from typing import Callable, Optional

import numpy as np

from ..model import BarNetwork, Plan
from .phases import action_phase

NEAR_DISTANCE = 0.2  # m


def placed_before(step, ai: int, phases: list) -> bool:
    """Is the step's element in place during action ``ai``: held by an earlier action (and so
    released), or built by an earlier action's phase (``Phase.builds``)? ``phases``: per action."""
    if step.actions[ai].attached == step.element:
        return False
    return any(prev.attached == step.element or phases[k].builds for k, prev in enumerate(step.actions[:ai]))


def displacements_near_robot(plan: Plan, network: BarNetwork, world, kin, model,
                             resolution: float, angle_step: float, poses: Optional[Callable] = None,
                             distance: float = NEAR_DISTANCE) -> list[Optional[float]]:
    """Per step of ``plan`` (in order) the largest displacement (m) of a built bar within ``distance``
    of the robot, tool or held bar along the step's trajectories (module doc); 0.0 when none is near,
    None for a step without trajectories or an infeasible partial structure.

    ``world``: a ``CollisionWorld`` of the cell and design (its scene is changed); ``model``: the
    design's ``StructuralModel``; ``poses(built)``: where the world stands the built bars (None: design).
    """
    from ..errors import StructureError

    ids = set(network.bar_ids)
    names = tuple(kin.joint_names)
    shapes: dict[frozenset, Optional[dict[int, float]]] = {}
    out: list[Optional[float]] = []
    built: list[int] = []
    for step in plan.steps:
        best: Optional[float] = None
        phases = [action_phase(a, f"$.data.steps[{step.index}].actions[{k}]") for k, a in enumerate(step.actions)]
        for ai, act in enumerate(step.actions):
            tr = act.trajectory
            if tr is None or not tr.points or sorted(tr.joint_names) != sorted(names):
                continue
            obstacles = set(built) & ids
            if placed_before(step, ai, phases) and step.element in ids:
                obstacles.add(step.element)
            key = frozenset(obstacles)
            if key not in shapes:
                try:
                    shape = model.deformed(sorted(key)) if key else None
                    shapes[key] = {} if shape is None else {b: db.max_displacement for b, db in shape.bars.items()}
                except StructureError:
                    shapes[key] = None
            disp = shapes[key]
            if disp is None:
                continue
            best = 0.0 if best is None else best
            world.set_built(sorted(key), poses(key) if poses is not None else None)
            if act.attached is not None and act.attached in ids and act.grasp is not None:
                world.attach(act.attached, act.grasp.matrix())
            else:
                world.detach()
            order = [b for b in sorted(disp, key=lambda b: -disp[b]) if disp[b] > best]
            if not order:
                continue
            idx = [list(tr.joint_names).index(n) for n in names]
            q = np.array([[p.joint_values[i] for i in idx] for p in tr.points], dtype=float)
            for qs in _samples(world, q, resolution, angle_step):
                near = world.near_built(qs, distance, order)
                if near:
                    best = max(best, max(disp[b] for b in near))
                    order = [b for b in order if disp[b] > best]
                    if not order:
                        break
        world.detach()
        out.append(best)
        if step.element in ids:
            built.append(step.element)
    return out


def _samples(world, q: np.ndarray, resolution: float, angle_step: float):
    """Every configuration of ``q`` and samples between consecutive ones at the given spacing."""
    yield q[0]
    for a, b in zip(q[:-1], q[1:]):
        n = world.segment_steps(a, b, resolution, angle_step)
        for j in range(1, n + 1):
            yield a + (b - a) * (j / n)


def record_displacements_near_robot(plan: Plan, network: BarNetwork, world, kin, model, resolution: float,
                                    angle_step: float, poses: Optional[Callable] = None) -> Plan:
    """``plan`` with ``Step.max_displacement_near_robot`` filled (solved plans with motion; others as they are)."""
    if plan.status != "solved" or not plan.steps or not plan.motion:
        return plan
    vals = displacements_near_robot(plan, network, world, kin, model, resolution, angle_step, poses)
    steps = [s.model_copy(update={"max_displacement_near_robot": None if v is None else float(f"{v:.12g}")})
             for s, v in zip(plan.steps, vals)]
    return plan.model_copy(update={"steps": steps})
